# d3p serve + d3p sim robot over DDS on loopback (lockstep = sim eval, the command stream through
# @foxglove/rosmsg2-serialization, clamps, enable topic, stale stop, bad input).
if(D3P_WITH_TORCH)
  add_test(NAME deploy_lockstep COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/lockstep.sh
           $<TARGET_FILE:d3p> ${CMAKE_BINARY_DIR}/ingest-judges ${CMAKE_BINARY_DIR}/deploy-lockstep 173)
  set_tests_properties(deploy_lockstep PROPERTIES FIXTURES_REQUIRED ingest_npm LABELS "deploy;judge"
                       TIMEOUT 300)
endif()
