# Ownership disputes: several claimants' records, keys and identities against one asset.
add_library(cagemark_dispute STATIC dispute.cpp)
target_link_libraries(cagemark_dispute PUBLIC cagemark_pipeline cagemark_evidence)
cagemark_warnings(cagemark_dispute)
