// nv2a-vsh
// A uniform, the %matmul4x4 macro and a MAC + ILU pair.
#mvp matrix4 96
%matmul4x4 oPos iPos #mvp
mul r0, iDiffuse, c100 + rcp r1.x, iDiffuse.w
mul oD0, r0, r1.x
