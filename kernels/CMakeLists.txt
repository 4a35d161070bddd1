# tbe::kernels: pure, allocation-free numeric kernels (std + xsimd only).
#
# src/*.cpp is compiled with the baseline flags. src/arch/<name>_<isa>.cpp holds the SIMD
# instantiations for one instruction set and gets that set's flags from its suffix:
#   _sse2.cpp       (none: SSE2 is the x86-64 baseline)
#   _avx2.cpp       -mavx2
#   _fma3_avx2.cpp  -mavx2 -mfma
#   _avx512f.cpp    -mavx512f -mavx2 -mfma
# Nothing is built with -march=native; xsimd::dispatch picks the set at run time.
file(GLOB TBE_KERNEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB TBE_KERNEL_ARCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/arch/*.cpp)

foreach(src ${TBE_KERNEL_ARCH_SOURCES})
  get_filename_component(stem ${src} NAME_WE)
  if(stem MATCHES "_fma3_avx2$")
    set(flags -mavx2 -mfma)
  elseif(stem MATCHES "_avx2$")
    set(flags -mavx2)
  elseif(stem MATCHES "_avx512f$")
    # GCC 12's avx512fintrin.h initialises its undefined vectors from themselves, which
    # -Wuninitialized reports once xsimd's exp inlines them.
    set(flags -mavx512f -mavx2 -mfma -Wno-uninitialized)
  elseif(stem MATCHES "_sse2$")
    set(flags "")
  else()
    message(FATAL_ERROR "kernels/src/arch/${stem}.cpp: name must end in _sse2, _avx2, "
                        "_fma3_avx2 or _avx512f")
  endif()
  # Unoptimised builds emit xsimd's small helpers (constants, bit casts, register wrappers) out
  # of line as weak symbols in every ISA object; the linker then keeps one copy for all, possibly
  # the -mavx512f one. Optimising these files in every configuration keeps them inlined, so each
  # object exports only its own ISA's kernels (check: nm -C on the object lists nothing else).
  list(APPEND flags $<$<CONFIG:Debug,MinSizeRel>:-O2>)
  set_source_files_properties(${src} PROPERTIES COMPILE_OPTIONS "${flags}")
endforeach()

add_library(tbe_kernels ${TBE_KERNEL_SOURCES} ${TBE_KERNEL_ARCH_SOURCES})
add_library(tbe::kernels ALIAS tbe_kernels)
target_include_directories(tbe_kernels PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                              $<INSTALL_INTERFACE:include>
                                       PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tbe_kernels PUBLIC xsimd)
# The scalar and SIMD paths round alike only if no compiler fuses a*b+c on its own (FMA where
# the SIMD code wants it is written as xsimd::fma).
target_compile_options(tbe_kernels PRIVATE -ffp-contract=off)
tbe_set_warnings(tbe_kernels)
set_target_properties(tbe_kernels PROPERTIES EXPORT_NAME kernels)
