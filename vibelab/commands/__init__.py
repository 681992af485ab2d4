"""Sub-commands of the ``vibelab`` console script, one module each (see :mod:`vibelab.cli`)."""
