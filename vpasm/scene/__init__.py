"""Scenes: what a vertex program runs on and what it draws.

`transforms` (the matrices TrackMatrixNV tracks), `meshes` (spheres, grids, OBJ/PLY files),
`terms` (lights, materials, the lecture's lighting terms, the camera), `layouts` (how those
become c[]: the built-in program and its c[] layouts), `files` (TOML scene files) and `render`
(pictures through moderngl).
"""
