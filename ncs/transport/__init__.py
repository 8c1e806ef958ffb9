"""Transports move role frames between roles; they never change them."""
