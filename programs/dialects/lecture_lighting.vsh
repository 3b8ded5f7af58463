; The lecture's lighting program (programs/lecture_lighting.vp) in DirectX 8's vs.1.1.
;
; Expects the same registers as the VP1.x program: v0 position, v2 normal, c0-c3 the
; modelview-projection rows, c4-c6 the inverse-transpose modelview rows, c32 the light
; direction L, c33 the half-angle vector H, c35.x diffuse (Md * Ld), c35.y ambient (Ma * La),
; c36 the specular colour, c38.x the specular power. Writes oPos and oD0.xyz.
vs.1.1
dcl_position v0                 ; DirectX 9 declarations: vpasm warns and reads v0, v2
dcl_normal v2
m4x4 oPos, v0, c0               ; transform the position
m3x3 r0.xyz, v2, c4             ; transform the normal
dp3 r1.x, c32, r0               // r1.x = L . N
dp3 r1.y, c33, r0               // r1.y = H . N
mov r1.w, c38.x                 ; r1.w = s
lit r2, r1
mad r3, c35.x, r2.y, c35.y      ; diffuse + ambient
mad oD0.xyz, c36, r2.z, r3      ; + specular
