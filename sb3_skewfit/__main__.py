"""``python -m sb3_skewfit COMMAND ...``: the same as the ``sb3_skewfit`` console script."""

from sb3_skewfit.zoo.cli import main

main()
