"""preview.view."""
