"""Experiment code (see README.md here); a package so that ``bench/`` can import it from the repository root."""
