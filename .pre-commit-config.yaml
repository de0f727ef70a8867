# pre-commit hooks that use the tools pip installed with the test extra (no code hosting needed):
#   pip install -e '.[test]' && pre-commit install
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --fix
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: ruff format
        language: system
        types: [python]
      - id: mypy
        name: mypy (public API and pipeline)
        entry: mypy
        language: system
        pass_filenames: false
        files: ^src/nonaffine/(api|pipeline)/|^src/nonaffine/__init__\.py$
      - id: layers
        name: imports only go down the layers
        entry: python -m pytest -q tests/test_layers.py
        language: system
        pass_filenames: false
        files: ^(src/nonaffine|workflows)/.*\.py$
