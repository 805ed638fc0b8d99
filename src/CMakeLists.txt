# One folder = one concern = one static library; dependencies point one way:
# json (std + nlohmann only: bounded scans of untrusted JSON) <- record, formats
# core <- mesh <- spectral/subdiv/metrics/registration/attacks <- watermark <- record <- pipeline
# record + subdiv <- registry; pipeline + registry <- bulk
foreach(dir core json ecc mesh spectral subdiv metrics registration attacks watermark record sync pipeline robustness registry bulk)
  add_subdirectory(${dir})
endforeach()
