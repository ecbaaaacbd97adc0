"""The applications on the library: the command line, the benchmark and parameter studies."""
