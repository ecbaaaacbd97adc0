"""Building and running diagrams from scenarios: the plan, the builders, the simulation, results, outputs, figures."""
