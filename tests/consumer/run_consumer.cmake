# ctest package_consumer (tests/CMakeLists.txt): install, configure, build and run the consumer.
file(REMOVE_RECURSE ${VIGIL_SCRATCH})
set(prefix ${VIGIL_SCRATCH}/prefix)
function(step)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "package_consumer: '${ARGN}' failed (${rc})")
  endif()
endfunction()
step(${CMAKE_COMMAND} --install ${VIGIL_BUILD_DIR} --prefix ${prefix})
step(${CMAKE_COMMAND} -S ${VIGIL_CONSUMER_SOURCE} -B ${VIGIL_SCRATCH}/build -G ${VIGIL_GENERATOR}
     -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${VIGIL_CXX_COMPILER}
     -DCMAKE_PREFIX_PATH=${prefix})
step(${CMAKE_COMMAND} --build ${VIGIL_SCRATCH}/build)
step(${VIGIL_SCRATCH}/build/vigil_consumer)
