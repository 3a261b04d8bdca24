"""Reference solutions: exact, analytic and tabulated."""
