# d3p::view -- `d3p view PATH`: a local read-only web page over a dataset, run, bundle or study
# (cpp-httplib; frames encoded by base's PNG and OpenCV's JPEG). The page (web/) and uPlot's
# dist files (`make deps` puts them in build-deps/view) are embedded at build time; without
# uPlot the page draws its plots with its own canvas code.
set(D3P_UPLOT_DIR "${PROJECT_SOURCE_DIR}/build-deps/view/node_modules/uplot" CACHE PATH
    "uPlot's npm package (make deps installs it)")
set(web ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(assets "/index.html|text/html|${web}/index.html"
           "/app.js|text/javascript|${web}/app.js"
           "/app.css|text/css|${web}/app.css")
set(asset_files ${web}/index.html ${web}/app.js ${web}/app.css)
if(EXISTS ${D3P_UPLOT_DIR}/dist/uPlot.iife.min.js AND EXISTS ${D3P_UPLOT_DIR}/dist/uPlot.min.css
   AND EXISTS ${D3P_UPLOT_DIR}/LICENSE)
  list(APPEND assets "/uplot.js|text/javascript|${D3P_UPLOT_DIR}/dist/uPlot.iife.min.js"
       "/uplot.css|text/css|${D3P_UPLOT_DIR}/dist/uPlot.min.css"
       "/uplot.LICENSE.txt|text/plain|${D3P_UPLOT_DIR}/LICENSE")
  list(APPEND asset_files ${D3P_UPLOT_DIR}/dist/uPlot.iife.min.js ${D3P_UPLOT_DIR}/dist/uPlot.min.css
       ${D3P_UPLOT_DIR}/LICENSE)
else()
  message(WARNING "d3p view: uPlot not found in ${D3P_UPLOT_DIR} (run `make deps`); "
                  "the page uses its built-in canvas plots")
endif()
string(REPLACE ";" "|" assets_arg "${assets}")
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/view_assets.cc
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/view_assets.cc
          "-DASSETS=${assets_arg}" -P ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  DEPENDS ${asset_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake VERBATIM)
d3p_module(view
  SOURCES server.cc connections.cc dataset_item.cc folders.cc util.cc ${CMAKE_CURRENT_BINARY_DIR}/view_assets.cc
  PUBLIC_DEPS Threads::Threads
  PRIVATE_DEPS d3p::base d3p::dataset d3p::augment nlohmann_json::nlohmann_json
               PkgConfig::HTTPLIB opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(d3p_view SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
