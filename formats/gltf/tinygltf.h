#pragma once
/// \file tinygltf.h
/// Internal to formats/gltf: the one way to include tinygltf. Every translation unit must see
/// the same configuration: TinyGLTF's inline members take the default image callbacks' addresses
/// unless these macros are set, and those would pull Debian libdraco.a's own copy of tinygltf
/// into the link (duplicate symbols). We never decode or write images: geometry only.
#ifndef TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE
#endif
#ifndef TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#endif
#ifndef TINYGLTF_NO_EXTERNAL_IMAGE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#endif
#include <tiny_gltf.h>
