# pre-commit hooks: the same lint and type check as .ci/run, with the versions installed by
# `pip install -e ".[dev]"` (local hooks, so no hook repository is fetched).
#   pip install pre-commit && pre-commit install      # once per clone
#   pre-commit run --all-files                        # by hand
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types: [python]
        files: ^(ocpkit|tests|benchmarks|examples)/
      - id: mypy
        name: mypy ocpkit
        # The whole package at once (as in CI), since a change in one module can break another.
        entry: mypy ocpkit
        language: system
        types: [python]
        files: ^ocpkit/
        pass_filenames: false
