"""The walking model: pure JAX physics over frozen pytrees; imports nothing above it."""
