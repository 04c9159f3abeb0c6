"""``teleor check``: static checks of a parsed program (diagnostics only; the AST is
never changed).  So far: names (symbols.py).  Types, modes, resource constraints and the
Z3 analysis of guards are still to come."""
