"""``FleetNavigate-v0``: MultiNavigate on many tables at once, every table stepped in one
compiled call (:mod:`envs.fleet.vector`), and a PettingZoo view of one table
(:mod:`envs.fleet.parallel`)."""
