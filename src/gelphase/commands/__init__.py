"""Sub-commands of the ``gelphase`` command line; each module has ``add_parser`` and ``run``."""
