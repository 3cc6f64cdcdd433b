"""The docs' generated parts: rc-wire-doc (the wire tables), rc-docs-pictures (the top README's pictures)."""
