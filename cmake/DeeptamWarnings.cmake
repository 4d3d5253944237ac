# Warning flags for project targets: deeptam_set_warnings(<target>).
function(deeptam_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wshadow -Wconversion -Wsign-conversion
                                           -Wdouble-promotion)
  if(DEEPTAM_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# lib/ and ports/ build without exceptions and RTTI (docs/style.md 2.3).
function(deeptam_embedded_flags target)
  deeptam_set_warnings(${target})
  target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-fno-exceptions -fno-rtti>)
endfunction()
