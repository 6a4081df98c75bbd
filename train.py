"""Train the overlap network (issue 5). Not yet implemented."""
import sys

if __name__ == "__main__":
    print("train.py: not yet implemented: the learned initialisation (DiffusionNet + DPFM head) "
          "lands with issue 5", file=sys.stderr)
    sys.exit(2)
