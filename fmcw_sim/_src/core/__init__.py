"""Physics kernels: plain numpy functions on arrays with documented shapes.

Nothing in this package imports YAML, pydantic, a CLI, plotting, torch or sionna
(``tests/test_layering.py`` checks it).
"""
