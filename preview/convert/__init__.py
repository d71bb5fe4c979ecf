"""preview.convert."""
