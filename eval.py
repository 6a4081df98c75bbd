"""Fold evaluation (issue 8). Not yet implemented."""
import sys

if __name__ == "__main__":
    print("eval.py: not yet implemented: fold evaluation lands with issue 8", file=sys.stderr)
    sys.exit(2)
