"""The scenario schema: typed YAML scenarios, their bounded reading and their multibody section."""
