# d3p::sim: task and expert tests (GoogleTest) and the Python judge of `d3p sim demos` output.
d3p_test(sim SOURCES task_test.cc expert_test.cc eval_test.cc metaworld_test.cc
         builtin_success_test.cc DEPS d3p::sim)
add_test(NAME sim_demos_judge
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/demos_judge.sh $<TARGET_FILE:d3p> ${CMAKE_BINARY_DIR})
set_tests_properties(sim_demos_judge PROPERTIES LABELS "sim;judge")
if(D3P_WITH_TORCH)
  add_test(NAME sim_closed_loop_beats_hold
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/closed_loop_test.sh $<TARGET_FILE:d3p>
                   ${CMAKE_BINARY_DIR}/test-work/closed-loop)
  set_tests_properties(sim_closed_loop_beats_hold PROPERTIES LABELS "sim;closed_loop" TIMEOUT 1800)
  add_test(NAME sim_peer_closed_loop_beats_floors
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/peer_closed_loop_test.sh $<TARGET_FILE:d3p>
                   ${CMAKE_BINARY_DIR}/test-work/peer-closed-loop)
  set_tests_properties(sim_peer_closed_loop_beats_floors PROPERTIES LABELS "sim;closed_loop"
                       TIMEOUT 1800)
endif()
