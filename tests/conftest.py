"""pytest configuration: the helpers live in ``helpers.py`` (``from helpers import ...``)."""
