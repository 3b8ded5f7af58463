"""Checking results: how far correct implementations may disagree (`tolerance`, from the spec's
precision clauses), the backends against each other (`crosscheck`), and a scene's lighting
against the fixed-function equation or OpenGL's own fixed-function pipeline on Mesa
(`lighting`, with `mesa` the independent witness).
"""
