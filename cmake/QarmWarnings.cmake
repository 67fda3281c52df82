# One place for the project's warning flags: every target calls qarm_set_warnings().
function(qarm_set_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow
    -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual
    -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
  if(QARM_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
