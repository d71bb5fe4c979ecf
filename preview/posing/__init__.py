"""preview.posing."""
