# One folder = one concern = one static library; dependencies point one way:
# json (std + nlohmann only: bounded scans of untrusted JSON) <- record, formats
# core <- mesh <- spectral/subdiv/metrics/registration/attacks <- watermark <- record <- pipeline
# record + subdiv <- registry <- scene; registration + metrics <- lod; scene + lod <- pipeline;
# pipeline + registry <- bulk; pipeline <- api (the public library); symmetry <- attacks, watermark;
# core <- evidence <- record; pipeline <- dispute
set(CAGEMARK_LIBRARIES core json evidence ecc mesh spectral subdiv metrics registration symmetry attacks
    watermark record sync lod registry scene pipeline dispute robustness bulk)
foreach(dir ${CAGEMARK_LIBRARIES})
  add_subdirectory(${dir})
  add_library(cagemark::${dir} ALIAS cagemark_${dir})
endforeach()
add_subdirectory(api)
