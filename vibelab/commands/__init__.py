"""Sub-commands of the ``vibelab`` console script, one module each (see :mod:`vibelab.cli`)."""

# the sub-command modules are imported by name (vibelab.cli.COMMAND_MODULES); the
# package itself exports nothing
__all__: list[str] = []
