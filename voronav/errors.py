"""Errors that mean "the input is wrong": the CLI prints them as one line, without a traceback."""


class InputError(ValueError):
    """Bad user input (a file, a field, a value). The message names what and what was expected."""
