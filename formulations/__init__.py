"""allocopt's allocation formulations, one module each.

This package depends on :mod:`allocopt`, never the reverse: the registry in
:mod:`allocopt.registry` imports a formulation's module only when it is asked for.
"""
