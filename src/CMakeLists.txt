# One folder = one concern = one static library; dependencies point one way:
# core <- mesh <- spectral/subdiv/metrics/registration/attacks <- watermark <- record <- pipeline
# record + subdiv <- registry; pipeline + registry <- bulk; core <- evidence <- record; pipeline <- dispute
foreach(dir core evidence ecc mesh spectral subdiv metrics registration attacks watermark record sync pipeline dispute robustness registry bulk)
  add_subdirectory(${dir})
endforeach()
