"""Errors that a user's input can cause.  The CLI prints them in one line, without a traceback."""


class UserError(Exception):
    """Base of the errors whose message is meant for the user."""


class ConfigurationError(UserError, ValueError):
    """An unknown experiment, component or parameter, a bad value, or a bad step or stop time."""
