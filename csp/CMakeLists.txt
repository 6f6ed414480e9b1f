# csp: the occam/transputer runtime. Depends on fmt only.
add_library(csp
  kernel.cpp
  channel.cpp
  link.cpp
  trace.cpp)
target_include_directories(csp PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(csp PUBLIC fmt::fmt)
