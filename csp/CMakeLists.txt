# csp: the occam/transputer runtime. Depends on fmt (the wall clock sleeps on a Linux futex).
add_library(csp
  kernel.cpp
  event.cpp
  process.cpp
  deadlock_report.cpp
  channel.cpp
  link.cpp
  trace.cpp
  realtime.cpp
  threads.cpp)
target_include_directories(csp PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(csp PUBLIC fmt::fmt Threads::Threads)
