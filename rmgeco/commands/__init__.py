"""The ``rmgeco`` subcommands that need more than a few lines, one module each."""
