"""One module per ``lang2ltl`` subcommand (see ``lang2ltl.cli``)."""
