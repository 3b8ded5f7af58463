"""Checking results: how far correct implementations may disagree (`tolerance`, from the spec's
precision clauses), the backends against each other (`crosscheck`), a scene's lighting
against the fixed-function equation or OpenGL's own fixed-function pipeline on Mesa
(`lighting`, with `mesa` the independent witness), and what each backend x policy costs and how
far it is from exact, in ulps and in the scene's own pixels and depth units (`tradeoff`,
`scene_metrics`).
"""
