"""The ``gimbalstab`` command line: thin commands that parse, call one library function and write."""

from gimbalstab.cli.app import app, main

__all__ = ["app", "main"]
