# A project that uses an installed cagemark:
#   cmake --install build --prefix /tmp/cagemark-install
#   cmake -S examples/consumer -B /tmp/consumer -DCMAKE_PREFIX_PATH=/tmp/cagemark-install
#   cmake --build /tmp/consumer && /tmp/consumer/consumer samples/vase.obj /tmp/vase.marked.obj
cmake_minimum_required(VERSION 3.20)
project(cagemark_consumer CXX)
find_package(cagemark 0.2 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE cagemark::cagemark)
