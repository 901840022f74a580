"""The ``undulate`` command installed by the wheel: the command line itself, from the extension."""

import sys

from . import _undulate


def main() -> None:
    """Runs ``undulate`` with this process's arguments and exits with its status."""
    sys.exit(_undulate._main(["undulate", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
