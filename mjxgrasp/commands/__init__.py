"""Subcommands of `mjxgrasp` (see mjxgrasp/cli.py for the contract)."""
