# One folder = one concern = one static library; dependencies point one way:
# core <- mesh <- spectral/subdiv/metrics/registration/attacks <- watermark <- record <- pipeline
# record + subdiv <- registry; pipeline + registry <- bulk; pipeline <- api (the public library)
set(CAGEMARK_LIBRARIES core ecc mesh spectral subdiv metrics registration symmetry attacks watermark record sync
    pipeline robustness registry bulk)
foreach(dir ${CAGEMARK_LIBRARIES})
  add_subdirectory(${dir})
  add_library(cagemark::${dir} ALIAS cagemark_${dir})
endforeach()
add_subdirectory(api)
