; Diffuse light in vs.1.1: v0 position, v2 normal, c0-c3 the transform, c4 the light.
vs.1.1
def c5, 0.1, 0.1, 0.1, 0.0      ; ambient; c5.w = 0 clamps N.L below
m4x4 oPos, v0, c0
dp3 r0.x, v2, c4
max r0.x, r0.x, c5.w
add oD0, r0.x, c5
