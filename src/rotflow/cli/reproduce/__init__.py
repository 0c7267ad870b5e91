"""Experiments that measure rotflow's choices and the paper's claims; each returns plain numbers."""
