"""``python -m delaymap`` runs the CLI (not when a spawned process, such as the report's
figure helper, imports this module as its parent's main module)."""

from .cli import entry

if __name__ == "__main__":
    entry()
