"""``python -m opaqueplan``: the command line, as the ``opaqueplan`` script runs it."""

from .cli import main

if __name__ == "__main__":
    main()
