"""Vehicle models: pure right-hand sides f(t, x, u, p)."""
