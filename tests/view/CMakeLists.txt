# d3p view (issue 17): the page in headless Chromium (Selenium), abuse of the HTTP API, a run
# folder growing under an open page, a real study and bundle, issue 33's slow clients, FIFOs,
# symlink swaps and Host checks on any loopback address; and the text of the PNG plots
# d3p writes (curves.png, the infer plot). Chromium, chromedriver and python3-selenium missing
# is a failure naming `make deps`, never a skip.
foreach(t browser abuse run_live hardening)
  add_test(NAME view_${t} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_py.sh ${t}_test.py
                                  $<TARGET_FILE:d3p> ${CMAKE_BINARY_DIR})
  set_tests_properties(view_${t} PROPERTIES LABELS view TIMEOUT 120)
endforeach()
if(D3P_WITH_TORCH)
  add_test(NAME view_study_bundle COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_py.sh
           study_bundle_test.py $<TARGET_FILE:d3p> ${CMAKE_BINARY_DIR})
  set_tests_properties(view_study_bundle PROPERTIES LABELS view TIMEOUT 180)
  add_executable(view_plot_text_find plot_text_find.cc)
  target_link_libraries(view_plot_text_find PRIVATE d3p::base PNG::PNG)
  add_test(NAME view_png_plots COMMAND bash -c "rm -rf \"$1\" && mkdir -p \"$1\" && bash \"$0\" \"$2\" \"$3\" \"$1\""
           ${CMAKE_CURRENT_SOURCE_DIR}/png_plots_test.sh ${CMAKE_BINARY_DIR}/test-work/view/png_plots
           $<TARGET_FILE:d3p> $<TARGET_FILE:view_plot_text_find>)
  set_tests_properties(view_png_plots PROPERTIES LABELS view TIMEOUT 180)
endif()
