"""The clients' shared way to fail: the check's name, what is wrong, exit 1."""

import sys
from pathlib import Path

NAME = Path(sys.argv[0]).stem


def fail(message):
    print(f"{NAME}: FAILED: {message}", file=sys.stderr)
    sys.exit(1)


def expect(condition, message):
    if not condition:
        fail(message)
