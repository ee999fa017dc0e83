# Lint gates, run on `git commit` once installed: `.venv/bin/pre-commit install`.
# Run them over everything: `.venv/bin/pre-commit run --all-files`.
#
# The hooks are local and use the project's venv (`.venv`, as in README.md): ruff and mypy
# come from `pip install -e ".[dev]"`, so the versions are the ones pyproject.toml pins, and
# mypy sees labkit's real dependencies. Settings live in pyproject.toml ([tool.ruff],
# [tool.mypy]); the masters in instructor/source are linted like the library.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
      - id: mypy
        name: mypy (labkit)
        # The whole package every time ([tool.mypy] packages), not only the staged files:
        # a change in one module can break the types of another.
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        files: ^(labkit/.*\.pyi?|pyproject\.toml)$
