"""Reporting: figures, the paper's numbers and the Markdown reports."""
