"""``arena soak``: seeded twin episodes with faults injected, and what became of each fault."""
