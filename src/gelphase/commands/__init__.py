"""Sub-commands of the ``gelphase`` command line; each module has ``add_parser`` and ``run``.

A command reports bad input (a missing or unreadable file, a file of the wrong kind, an invalid
value) by raising :class:`CommandError` (or :class:`~gelphase.ParameterError` from the library);
:func:`gelphase.cli.main` prints it as one line on stderr and exits with status 2. Any other
exception is a bug and keeps its traceback.
"""


class CommandError(Exception):
    """Bad input to a ``gelphase`` command; the message names the input and the problem."""
