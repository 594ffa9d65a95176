"""Errors that mean "the input is wrong" (the CLI prints them as one line, without a traceback),
and errors that every later episode would meet too (the evaluation stops at once)."""


class InputError(ValueError):
    """Bad user input (a file, a field, a value). The message names what and what was expected."""


class FatalError(RuntimeError):
    """An error no later episode can avoid (an LLM endpoint that is unreachable or rejects the
    key): the evaluation stops instead of recording failed or fallback episodes. The message
    names what failed and why, in one line."""
