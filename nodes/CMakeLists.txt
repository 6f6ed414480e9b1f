# nodes: the juggler's processes and algorithms. Depends on csp, sim and topology.
add_library(nodes algorithms.cpp juggler.cpp scenario.cpp)
target_include_directories(nodes PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(nodes PUBLIC csp sim topology fmt::fmt)
