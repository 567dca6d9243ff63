# triax_core: Status, Result, math types, units, Rng. Needs: std, Eigen.
file(GLOB TRIAX_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cc)
add_library(triax_core STATIC ${TRIAX_CORE_SOURCES})
target_include_directories(triax_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(triax_core PUBLIC Eigen3::Eigen Threads::Threads)

# triax_dem: the DEM engine. Needs: core. Knows nothing of SQL or gRPC.
file(GLOB TRIAX_DEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dem/*.cc)
add_library(triax_dem STATIC ${TRIAX_DEM_SOURCES})
target_link_libraries(triax_dem PUBLIC triax_core PRIVATE spdlog::spdlog)
# No contraction of a*b+c into FMA and no errno from sqrt (so that sqrt loops vectorize): the
# pair kernel (pair_kernel.cc) is compiled for AVX2 and for the baseline, picked at run time,
# and both give bit-identical results.
target_compile_options(triax_dem PRIVATE -ffp-contract=off -fno-math-errno)
# The kernels' selects compute both sides; without this GCC will not speculate a division
# that might raise an FP exception flag, and leaves the loop scalar. Values are unchanged.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/dem/pair_kernel.cc PROPERTIES
                            COMPILE_OPTIONS -fno-trapping-math)

# triax_protocol: generation, compaction, shear, measurements. Needs: dem, core.
file(GLOB TRIAX_PROTOCOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/triaxial/*.cc)
add_library(triax_protocol STATIC ${TRIAX_PROTOCOL_SOURCES})
target_link_libraries(triax_protocol PUBLIC triax_dem triax_proto_msgs PRIVATE spdlog::spdlog)

# triax_analysis: CSL fits, RVE error, Pareto front, the study's analyses (study.h: jobs ->
# AnalysisReport messages); pure functions. Needs: core, proto messages.
file(GLOB TRIAX_ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/analysis/*.cc)
add_library(triax_analysis STATIC ${TRIAX_ANALYSIS_SOURCES})
target_link_libraries(triax_analysis PUBLIC triax_core triax_proto_msgs PRIVATE fmt::fmt)
