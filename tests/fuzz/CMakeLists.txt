# tests/fuzz: libFuzzer harnesses, built when -DPATCHPANEL_FUZZ=ON (clang). `tools/dev fuzz`
# builds them with ASan and UBSan and runs them with the seeds and dictionary here.
add_executable(topology_fuzz topology_fuzz.cpp)
target_link_libraries(topology_fuzz PRIVATE nodes)
target_link_options(topology_fuzz PRIVATE -fsanitize=fuzzer)
