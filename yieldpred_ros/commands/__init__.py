"""One module per `yieldpred` subcommand: add_arguments(parser) and run(args) -> int."""
