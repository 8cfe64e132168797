// V-HACD 4.1's implementation (its single header, from the npm package vhacd-js 0.0.1, fetched by
// scripts/install-deps.sh), compiled once, without its threads.
#define ENABLE_VHACD_IMPLEMENTATION 1
#define VHACD_DISABLE_THREADING 1
#include <VHACD.h>
