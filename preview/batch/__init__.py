"""preview.batch."""
