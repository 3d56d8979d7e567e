"""``python -m legdet``: the ``legdet`` command."""

from legdet.cli.main import main

main()
