# Cage readers/writers (OBJ with OpenSubdiv tags, OFF, PLY) and format dispatch.
add_library(cagemark_formats STATIC
  asset.cpp
  cage_io.cpp
  detect.cpp
  rewrite.cpp
  scalar.cpp
  suspect_read.cpp
  text/text_scan.cpp
  obj/obj_reader.cpp
  obj/obj_tags.cpp
  obj/obj_writer.cpp
  off/off.cpp
  ply/ply_header.cpp
  ply/ply_reader.cpp
  ply/ply_writer.cpp)
target_include_directories(cagemark_formats PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cagemark_formats PUBLIC cagemark_mesh cagemark_json nlohmann_json::nlohmann_json)
cagemark_warnings(cagemark_formats)

# USD ASCII (.usda) layers: one cage per plain Mesh prim, points rewritten in place.
target_sources(cagemark_formats PRIVATE
  usd/usda_lexer.cpp
  usd/usda_scan.cpp
  usd/usda_values.cpp
  usd/usda_mesh.cpp
  usd/usda_asset.cpp
  usd/usda_writer.cpp)

# USD crate layers (.usdc; LZ4 blocks from Debian's liblz4), USDZ packages and layer stacks.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
target_sources(cagemark_formats PRIVATE
  usd/crate_bytes.cpp
  usd/crate_file.cpp
  usd/crate_values.cpp
  usd/crate_mesh.cpp
  usd/crate_asset.cpp
  usd/usd_layer.cpp
  usd/layer_stack.cpp
  usd/usdz.cpp
  usd/usdz_asset.cpp)
target_link_libraries(cagemark_formats PRIVATE PkgConfig::LZ4)

# glTF 2.0 / GLB (tinygltf, implementation in gltf/tinygltf_impl.cpp only, with Draco decoding)
# and Draco .drc. Static Draco (no stb: images are never decoded), and never Draco's own glTF
# I/O in the same binary: libdraco carries an older tinygltf (see debian-dependencies.md).
find_package(draco 1.5 REQUIRED)
target_sources(cagemark_formats PRIVATE
  gltf/tinygltf_impl.cpp
  gltf/gltf_document.cpp
  gltf/gltf_accessor.cpp
  gltf/gltf_read.cpp
  gltf/gltf_placements.cpp
  gltf/gltf_guard.cpp
  gltf/gltf_writer.cpp
  gltf/gltf_draco_write.cpp
  gltf/gltf_container.cpp
  gltf/gltf_meshopt.cpp
  gltf/gltf_fresh.cpp
  gltf/weld.cpp
  draco/draco_codec.cpp
  draco/draco_polygons.cpp
  draco/drc_asset.cpp
  draco/draco_attack.cpp)
target_link_libraries(cagemark_formats PRIVATE draco::draco_static)
# EXT_meshopt_compression (gltfpack -c/-cc, glTF-Transform `meshopt`): libmeshoptimizer's decoders
# and encoders (Debian ships only the shared library, with a CMake config).
find_package(meshoptimizer REQUIRED)
target_link_libraries(cagemark_formats PRIVATE meshoptimizer::meshoptimizer)
