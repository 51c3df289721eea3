"""``python -m gimbalstab``: the same as the ``gimbalstab`` script."""

from gimbalstab.cli import main

main()
