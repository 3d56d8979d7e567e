"""``python -m legdet``: the ``legdet`` command."""

from legdet.cli.main import main

if __name__ == "__main__":  # Dask's worker processes import this module again: never run twice
    main()
