"""preview.checks."""
