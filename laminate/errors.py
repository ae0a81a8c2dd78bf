"""The one error type user input problems raise, so every CLI can report them in one line."""


class InputError(ValueError):
    """Bad user input: the message names the field and what is allowed."""
