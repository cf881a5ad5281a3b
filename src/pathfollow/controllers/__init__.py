"""Lateral controllers behind one interface (reset, compute)."""
