"""preview.output."""
