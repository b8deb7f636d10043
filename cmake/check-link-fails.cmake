# cmake -DCXX=<driver> -DRSP=<response file> -DEXPECT=<text> -DSTAMP=<file> -DNAME=<check>
#       -P check-link-fails.cmake
# Links with `CXX @RSP` and succeeds only if that link fails with EXPECT in
# its messages (see ropegrip_expect_link_failure in FirmwareImage.cmake).
execute_process(COMMAND ${CXX} @${RSP}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0)
  message(FATAL_ERROR "${NAME}: the link succeeded but must fail (\"${EXPECT}\")")
endif()
string(FIND "${out}${err}" "${EXPECT}" at)
if(at EQUAL -1)
  message(FATAL_ERROR "${NAME}: the link failed, but not with \"${EXPECT}\":\n${out}${err}")
endif()
string(REGEX MATCH "[^\n]*${EXPECT}[^\n]*" line "${out}${err}")
message(STATUS "${NAME}: fails to link as it must: ${line}")
file(TOUCH ${STAMP})
