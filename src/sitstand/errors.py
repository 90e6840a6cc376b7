"""The one exception type that means "the user's input is wrong"."""


class InputError(ValueError):
    """Bad input: the message is one line naming the file, the field and what is wrong.

    The command line prints it without a traceback and exits with status 2.
    """
