# tbe::kernels: pure, allocation-free numeric kernels (placeholder until the kernels land).
file(GLOB TBE_KERNEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tbe_kernels ${TBE_KERNEL_SOURCES})
add_library(tbe::kernels ALIAS tbe_kernels)
target_include_directories(tbe_kernels PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                              $<INSTALL_INTERFACE:include>)
target_link_libraries(tbe_kernels PUBLIC xsimd)
tbe_set_warnings(tbe_kernels)
