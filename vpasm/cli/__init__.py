"""The command line (``vpasm``): the entry point (`main`) and one module per group of commands."""

from .main import main

__all__ = ["main"]
