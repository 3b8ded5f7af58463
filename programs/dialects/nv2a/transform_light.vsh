// nv2a-vsh
// Transform and light in the nv2a-vsh text: uniforms, %matmul4x4, %norm3 and a paired slot.
//
// Expects iPos (v0), iNormal (v2), iDiffuse (v3); c96-c99 (#mvp) the modelview-projection
// rows, c100 (#light) the light direction, c101 (#ambient) the ambient colour.
// Writes oPos, oD0 and oD1.
#mvp matrix4 96
#light vector 100
#ambient vector 101
%matmul4x4 oPos iPos #mvp
%norm3 r2 iNormal r0
dp3 r3.x, r2, #light
max r3.x, r3.x, -r3.x + rsq r1.w, r2.x      ; |N.L| beside an ILU operation
mad oD0, iDiffuse, r3.x, #ambient
mov oD1, r1.w
