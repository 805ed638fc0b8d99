# Linear, bounded scanning of untrusted JSON (records, glTF): depth, value count, duplicate keys
# and the canonical text a record's MAC covers, before any document is built. nlohmann only.
add_library(cagemark_json STATIC bounded_json.cpp)
target_include_directories(cagemark_json PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(cagemark_json PUBLIC nlohmann_json::nlohmann_json)
cagemark_warnings(cagemark_json)
