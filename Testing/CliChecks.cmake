# Shared by the command-line test scripts (RunCli, RunCliArgs, RunExample).

# Fails unless a run exited with status 1, wrote exactly one line on stderr
# (`err`, stripped) matching `expected`, and left no file at `output`.
function(cq_check_one_line_error rc err expected output)
  string(FIND "${err}" "\n" newline)
  if (NOT rc EQUAL 1 OR NOT newline EQUAL -1 OR NOT err MATCHES "${expected}")
    message(FATAL_ERROR "expected exit 1 and one line matching '${expected}', got ${rc}:\n${err}")
  endif ()
  if (EXISTS "${output}")
    message(FATAL_ERROR "a failed run left ${output} behind")
  endif ()
  message(STATUS "refused as expected: ${err}")
endfunction()
