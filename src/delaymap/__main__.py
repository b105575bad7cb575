"""``python -m delaymap`` runs the CLI."""

from .cli import entry

entry()
