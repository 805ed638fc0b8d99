# One folder = one concern = one static library; dependencies point one way:
# core <- mesh <- spectral/subdiv/metrics/registration/attacks <- watermark <- record <- pipeline
foreach(dir core ecc mesh spectral subdiv metrics registration attacks watermark record sync pipeline robustness)
  add_subdirectory(${dir})
endforeach()
