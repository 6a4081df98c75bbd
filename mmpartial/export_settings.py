"""The ONNX opsets of :mod:`mmpartial.export`, in a module of their own so that the command line
(``mmpartial export-onnx --help``) reads them without importing torch."""

ONNX_OPSET = 17  # the default opset of the export
MIN_OPSET = 16  # the least with ScatterElements reduction="add" (the sparse products)
