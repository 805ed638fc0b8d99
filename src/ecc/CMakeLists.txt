add_library(cagemark_ecc STATIC convolutional.cpp viterbi.cpp joint.cpp repetition.cpp
                               interleaver.cpp)
target_link_libraries(cagemark_ecc PUBLIC cagemark_core)
cagemark_warnings(cagemark_ecc)
