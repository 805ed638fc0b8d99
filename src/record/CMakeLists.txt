add_library(cagemark_record STATIC record.cpp record_check.cpp)
target_link_libraries(cagemark_record PUBLIC cagemark_watermark cagemark_json cagemark_evidence
                      nlohmann_json::nlohmann_json)
cagemark_warnings(cagemark_record)
