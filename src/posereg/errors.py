"""The one error type for user mistakes: bad input files and bad params."""


class PoseregError(Exception):
    """A mistake in what the user gave us; the stage prints it as one line and exits non-zero."""
