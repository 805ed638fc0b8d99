# One folder = one concern = one static library; dependencies point one way:
# core <- mesh <- spectral/subdiv/metrics/registration/attacks <- watermark <- record <- pipeline
# record + subdiv <- registry <- scene; registration + metrics <- lod; scene + lod <- pipeline;
# pipeline + registry <- bulk
foreach(dir core ecc mesh spectral subdiv metrics registration attacks watermark record sync lod registry scene pipeline robustness bulk)
  add_subdirectory(${dir})
endforeach()
