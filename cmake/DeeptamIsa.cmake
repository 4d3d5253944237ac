# One option per ISA path. An option defaults ON only when the compiler accepts its flags and one
# of its intrinsics (check_cxx_source_compiles; never try_run). ISA flags go on the OBJECT library
# of that path only; global flags stay at the baseline (docs/style.md 2.6).
include(CheckCXXSourceCompiles)

set(DEEPTAM_ARCH "other")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(DEEPTAM_ARCH "x86_64")
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(DEEPTAM_ARCH "aarch64")
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^arm")
  set(DEEPTAM_ARCH "armv7")
endif()

# deeptam_probe_isa(<NAME> <flags> <source>): defines DEEPTAM_ENABLE_<NAME> and DEEPTAM_<NAME>_FLAGS.
function(deeptam_probe_isa name flags source)
  set(CMAKE_REQUIRED_FLAGS "${flags}")
  set(CMAKE_REQUIRED_QUIET ON)
  check_cxx_source_compiles("${source}" DEEPTAM_COMPILER_HAS_${name})
  option(DEEPTAM_ENABLE_${name} "Build the ${name} kernels" ${DEEPTAM_COMPILER_HAS_${name}})
  if(DEEPTAM_ENABLE_${name} AND NOT DEEPTAM_COMPILER_HAS_${name})
    message(STATUS "deeptam: compiler lacks ${name} (${flags}); turning DEEPTAM_ENABLE_${name} OFF")
    set(DEEPTAM_ENABLE_${name} OFF CACHE BOOL "" FORCE)
  endif()
  separate_arguments(flag_list UNIX_COMMAND "${flags}")
  set(DEEPTAM_${name}_FLAGS ${flag_list} PARENT_SCOPE)
  message(STATUS "deeptam: ISA ${name}: ${DEEPTAM_ENABLE_${name}}")
endfunction()

if(DEEPTAM_ARCH STREQUAL "x86_64")
  deeptam_probe_isa(SSE41 "-msse4.1"
    "#include <smmintrin.h>\nint main(){__m128i a=_mm_set1_epi32(1);return _mm_extract_epi32(_mm_mullo_epi32(a,a),0)-1;}")
  deeptam_probe_isa(AVX2 "-mavx2 -mfma"
    "#include <immintrin.h>\nint main(){__m256i a=_mm256_set1_epi16(1);return _mm256_extract_epi32(_mm256_madd_epi16(a,a),0)-2;}")
  deeptam_probe_isa(AVX512VNNI "-mavx512f -mavx512bw -mavx512vl -mavx512vnni"
    "#include <immintrin.h>\nint main(){__m512i a=_mm512_set1_epi8(1);__m512i s=_mm512_dpbusd_epi32(_mm512_setzero_si512(),a,a);return _mm512_reduce_add_epi32(s)-64;}")
elseif(DEEPTAM_ARCH STREQUAL "aarch64")
  deeptam_probe_isa(NEON "-march=armv8-a"
    "#include <arm_neon.h>\nint main(){int32x4_t a=vdupq_n_s32(1);return vgetq_lane_s32(vaddq_s32(a,a),0)-2;}")
  deeptam_probe_isa(NEON_DOT "-march=armv8.2-a+dotprod"
    "#include <arm_neon.h>\nint main(){int8x16_t a=vdupq_n_s8(1);int32x4_t s=vdotq_s32(vdupq_n_s32(0),a,a);return vgetq_lane_s32(s,0)-4;}")
elseif(DEEPTAM_ARCH STREQUAL "armv7")
  deeptam_probe_isa(NEON "-mfpu=neon"
    "#include <arm_neon.h>\nint main(){int32x4_t a=vdupq_n_s32(1);return vgetq_lane_s32(vaddq_s32(a,a),0)-2;}")
endif()
