"""Motion planning (paper §V-A): state lattice, motion primitives, cost map, search."""
