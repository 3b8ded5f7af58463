"""Checking results: how far correct implementations may disagree (`tolerance`, from the spec's
precision clauses), the backends against each other (`crosscheck`), and a scene's lighting
against the fixed-function equation (`lighting`).
"""
