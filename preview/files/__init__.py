"""preview.files."""
