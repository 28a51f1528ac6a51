"""``python -m etde …``: the etde command line, run in this process by the
same code as the ``etde`` binary (``python -m etde --help``)."""

import sys

from . import _etde


def main() -> int:
    """Run the command line on ``sys.argv[1:]``; the exit code."""
    return _etde.cli_main(["etde", *sys.argv[1:]])


if __name__ == "__main__":
    sys.exit(main())
