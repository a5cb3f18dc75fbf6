"""The digital twin: pymunk physics of the table, a synthetic overhead camera
and a simulated radio, behind the same backend interfaces as the hardware."""
