# One test binary per folder; each folder's *_test.cc files are picked up by glob.
function(triax_test_folder name folder)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cc)
  if(srcs)
    add_executable(${name} ${srcs})
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main GTest::gmock)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

triax_test_folder(core_tests core triax_core)
triax_test_folder(dem_tests dem triax_dem)
triax_test_folder(triaxial_tests triaxial triax_protocol)
