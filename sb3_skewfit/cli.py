"""The ``sb3_skewfit`` command line, kept at this path for ``python -m sb3_skewfit.cli``; it lives
in :mod:`sb3_skewfit.zoo.cli`."""

from sb3_skewfit.zoo.cli import main

__all__ = ["main"]

if __name__ == "__main__":
    main()
