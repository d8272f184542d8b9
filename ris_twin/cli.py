"""The ``ris-twin`` command."""
import sys


def main(argv=None) -> int:
    print("ris-twin: nothing yet")
    return 0


if __name__ == "__main__":
    sys.exit(main())
