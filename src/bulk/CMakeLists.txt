# Bulk marking and verification: batch embed into a registry, 1:N identification over many
# suspects (oneTBB), and the HTML report's evidence (heat-map SVG, glTF with COLOR_0).
add_library(cagemark_bulk STATIC
  inputs.cpp
  identify.cpp
  identify_plan.cpp
  basis_cache.cpp
  collusion.cpp
  batch_embed.cpp
  bulk_verify.cpp
  evidence.cpp
  glb.cpp
  report_html.cpp)
target_link_libraries(cagemark_bulk PUBLIC cagemark_pipeline cagemark_registry PRIVATE cagemark_metrics TBB::tbb)
cagemark_warnings(cagemark_bulk)
