"""The runtime: backend protocols, messages, and (later) the mission loop."""
