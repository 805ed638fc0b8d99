# Evidence that others can check: Ed25519 identity keys and RFC 3161 timestamps (OpenSSL 3's
# EVP and TS APIs), and the TSA's HTTP transport (libcurl). Depends on core only.
find_package(CURL REQUIRED)
add_library(cagemark_evidence STATIC identity.cpp timestamp.cpp)
target_link_libraries(cagemark_evidence PUBLIC cagemark_core PRIVATE OpenSSL::Crypto CURL::libcurl)
cagemark_warnings(cagemark_evidence)
