"""preview.watch."""
