# pre-commit install  (then every commit runs these; `pre-commit run --all-files` runs them on the tree)
repos:
  - repo: https://github.com/pre-commit/pre-commit-hooks
    rev: v5.0.0
    hooks:
      - id: trailing-whitespace
      - id: end-of-file-fixer
        exclude: ^tests/goldens/
      - id: check-toml
      - id: check-added-large-files
        args: ["--maxkb=2000"]
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7  # the ruff release this configuration was written against
    hooks:
      - id: ruff
      - id: ruff-format
  - repo: local
    hooks:
      # mypy from the project's environment (pip install -e ".[dev]"), so it sees the installed
      # NumPy and Mitsuba stubs and reads [tool.mypy] from pyproject.toml.
      - id: mypy
        name: mypy
        entry: python3 -m mypy
        language: system
        types: [python]
        pass_filenames: false
