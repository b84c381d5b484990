#ifndef TVRAY_SKIP_METHOD_H
#define TVRAY_SKIP_METHOD_H
/* The skipping methods, structure by traversal: the one list the host
 * (tvray::skip_method in host/skip/skipping.cpp) and the render kernel share.
 * render_skip.cl is built once per method with -DTVRAY_SKIP_METHOD=<value>;
 * TVRAY_SKIP_NONE is the naive renderer (render_naive.cl). Common subset of
 * C and OpenCL C: preprocessor constants, so that the kernel's #if picks
 * the one traversal it compiles. */
#define TVRAY_SKIP_NONE 0
#define TVRAY_SKIP_OCTREE_RESTART 1
#define TVRAY_SKIP_OCTREE_STACK 2
#define TVRAY_SKIP_KD_RESTART 3
#define TVRAY_SKIP_KD_BACKTRACK 4
#define TVRAY_SKIP_KD_STACK 5
#define TVRAY_SKIP_MACROCELL_DDA 6
#define TVRAY_SKIP_DISTMAP_LEAP 7
#endif
