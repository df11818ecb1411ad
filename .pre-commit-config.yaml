# pre-commit hooks: `pip install pre-commit && pre-commit install` once, then every commit is
# checked with the same pinned tools the test suite uses (tests/core/test_lint.py); they come
# from the venv that `python3 python/bootstrap.py --test` makes, so no hook is downloaded.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check --fix
        entry: .venv/bin/ruff check --fix
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format
        language: system
        types: [python]
      - id: clang-format
        name: clang-format -i
        entry: .venv/bin/clang-format -i
        language: system
        types_or: [c++, c]
        files: ^(src|tests/core/cpp)/
