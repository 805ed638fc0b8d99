add_library(cagemark_pipeline STATIC suspect.cpp embed.cpp verify.cpp convert.cpp attack.cpp inspect.cpp compare.cpp refine.cpp)
target_link_libraries(cagemark_pipeline PUBLIC cagemark_record cagemark_watermark cagemark_registration
                      cagemark_metrics cagemark_sync cagemark_formats cagemark_attacks)
cagemark_warnings(cagemark_pipeline)
