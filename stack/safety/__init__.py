"""Safety: the collision monitor (circle rules, override, replanning when held)."""
