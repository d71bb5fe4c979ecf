"""preview.inputs."""
