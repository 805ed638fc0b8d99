# One folder = one concern = one static library; dependencies point one way:
# core <- mesh <- spectral/subdiv/metrics/registration/attacks <- watermark <- pipeline
foreach(dir core ecc mesh spectral subdiv metrics registration attacks watermark pipeline)
  add_subdirectory(${dir})
endforeach()
