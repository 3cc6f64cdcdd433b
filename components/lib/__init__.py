"""The shared library layer: pure cores the components have in common (no Zenoh, no console script).
Its modules, one line each: README.md beside this package.
"""
