# The studio's receive path at the link's full rate. Its own main (prints the
# link budget first), so not ropegrip_benchmark's benchmark_main.
add_executable(studio_link_model_bench link_model_bench.cpp)
target_link_libraries(studio_link_model_bench PRIVATE ropegrip_studio_link ropegrip_studio_model
                      ropegrip_studio_record benchmark::benchmark ropegrip_warnings)
