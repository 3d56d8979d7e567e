# Local hooks only: they run the tools of the project's own .venv (make install), no downloads.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: .venv/bin/ruff check --fix
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format
        language: system
        types: [python]
      - id: mypy
        name: mypy --strict
        entry: .venv/bin/mypy
        language: system
        types: [python]
        pass_filenames: false
      - id: trailing-whitespace
        name: trailing whitespace
        entry: .venv/bin/trailing-whitespace-fixer
        language: system
        types: [text]
      - id: end-of-file-fixer
        name: end of file
        entry: .venv/bin/end-of-file-fixer
        language: system
        types: [text]
      - id: check-added-large-files
        name: no large files
        entry: .venv/bin/check-added-large-files --maxkb=500
        language: system
