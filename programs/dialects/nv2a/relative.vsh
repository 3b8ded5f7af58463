// nv2a-vsh
// Relative addressing both ways round (c[A0+N], c[N+A0]), expp/logp, dst, lit and a pair
// whose ILU writes r1.
//
// Expects v0 the position, v1.x an index into a table at c110 (c[A0+110]), c96-c99 the
// transform rows. Writes oPos, oD0, oT0 and oFog.
dp4 oPos.x, v0, c96
dp4 oPos.y, v0, c97
dp4 oPos.z, v0, c98
dp4 oPos.w, v0, c99
arl a0, v1.x
mov r0, c[A0+110]
mul r2, r0, c[111+A0] + expp r1.xy, v1.x
logp r3, r0.w
dst r4, r3, r1
lit r5, r4
mul oD0, r5, c[A0+112]
mov oT0.xy, r1
mov oFog, r3.z
