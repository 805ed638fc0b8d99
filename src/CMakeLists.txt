# One folder = one concern = one static library; dependencies point one way:
# core <- mesh <- spectral/subdiv/metrics/registration/attacks <- watermark <- record <- pipeline
# record + subdiv <- registry; pipeline + registry <- bulk
foreach(dir core ecc mesh spectral subdiv metrics registration symmetry attacks watermark record sync pipeline robustness registry bulk)
  add_subdirectory(${dir})
endforeach()
