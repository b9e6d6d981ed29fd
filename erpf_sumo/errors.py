"""Errors the CLI reports as a one-line message (no traceback) with exit code 2."""

from __future__ import annotations


class UserError(Exception):
    """Bad input from the user: a missing file, a malformed config, an unknown name.

    The message must say what was wrong and how to fix it.
    """
