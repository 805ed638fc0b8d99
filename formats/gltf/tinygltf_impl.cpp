// The one translation unit that compiles tinygltf's implementation (about 14 s), with Draco
// decoding of KHR_draco_mesh_compression primitives. Images are never decoded or loaded (see
// tinygltf.h): cagemark needs the geometry only, and external images are copied as files on
// write, never parsed.
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_ENABLE_DRACO
#include "formats/gltf/tinygltf.h"
