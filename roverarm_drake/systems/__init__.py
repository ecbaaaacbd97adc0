"""The package's LeafSystems, one a module."""
