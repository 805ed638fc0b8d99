# The record registry: one SQLite file (Debian's libsqlite3, WAL mode) holding the authenticated
# JSON records, indexed columns, and per cage shape signatures in an R*Tree for range queries.
find_package(SQLite3 REQUIRED)
find_package(simdjson REQUIRED)  # Debian libsimdjson-dev: the check's reading of record texts
add_library(cagemark_registry STATIC sqlite_db.cpp signature.cpp registry.cpp log.cpp)
target_link_libraries(cagemark_registry PUBLIC cagemark_record cagemark_evidence cagemark_subdiv PRIVATE SQLite::SQLite3 simdjson::simdjson TBB::tbb)
cagemark_warnings(cagemark_registry)
