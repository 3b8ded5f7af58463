// A DirectX 8.0 vs.1.0 shader through the C preprocessor: #define names the registers, #if
// picks the fog, def sets constants; exp (full precision) gives an exponential fog factor.
//
// Expects v0 the position, v3 the diffuse colour, c0-c3 the modelview-projection rows,
// c8.x the fog density (as a power of two: fog = 2^(-density * z)). Writes oPos, oD0, oFog.
vs.1.0
#define POSITION v0
#define COLOUR   v3
#define MVP      c0
#define EXP_FOG  1

def c9, -1.0, 0.5, 0.0, 1.0     /* c9.x = -1 */
m4x4 r0, POSITION, MVP
mov oPos, r0
mov oD0, COLOUR
#if EXP_FOG
mul r1.x, r0.z, c8.x            ; density * z
mul r1.x, r1.x, c9.x            ; negated
exp r2, r1.x                    ; 2^(-density * z), full precision
mov oFog, r2.x
#else
mov oFog, c9.w
#endif
