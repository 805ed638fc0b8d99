# One folder = one concern = one static library; dependencies point one way:
# core <- mesh <- spectral/subdiv/metrics/registration/attacks <- watermark <- record <- pipeline
# record + subdiv <- registry; pipeline + registry <- bulk; pipeline <- api (the public library)
# core <- evidence <- record; pipeline <- dispute
set(CAGEMARK_LIBRARIES core evidence ecc mesh spectral subdiv metrics registration attacks watermark record sync
    pipeline dispute robustness registry bulk)
foreach(dir ${CAGEMARK_LIBRARIES})
  add_subdirectory(${dir})
  add_library(cagemark::${dir} ALIAS cagemark_${dir})
endforeach()
add_subdirectory(api)
