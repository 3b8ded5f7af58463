// nv2a-vsh
// One slot after another holding a MAC and an ILU operation ('+', around line breaks too),
// rgba swizzles, negation and partial swizzles (.xy is .xyyy).
mov r0, v0 + rcp r1.x, v0.w
mul r2, r0, r1.x
   +
rsq r1.y, v0.z
mad r3, r2, c96, -r1.y
dp4 oPos.x, r3, c97
dp4 oPos.y, r3.yxzw, c97 + rcc r1.z, c97.w
dp4 oPos.z, r3, c98
dp4 oPos.w, r3.rgba, c99
mov oD0.xy, r1.xy
sge oD0.zw, r3, c100
slt oT1, -r3.zw, c100.x
min r4, r3, r2
max oT2, r4, -c101
dph oT3, r4, c101 + mov r1, v3
add oB0, r1, r1.w
