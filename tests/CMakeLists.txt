# One doctest binary per library; ctest runs each test case on its own (doctest_discover_tests).
include(doctest)

add_executable(csp_tests
  main.cpp
  csp/channel_test.cpp
  csp/alt_test.cpp
  csp/timer_test.cpp
  csp/poison_test.cpp
  csp/buffer_test.cpp
  csp/link_test.cpp
  csp/compute_test.cpp
  csp/deadlock_test.cpp
  csp/trace_test.cpp
  csp/codec_test.cpp
  csp/spawn_test.cpp)
target_link_libraries(csp_tests PRIVATE csp doctest::doctest)
doctest_discover_tests(csp_tests TEST_PREFIX "csp: ")
