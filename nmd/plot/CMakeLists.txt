# nmd::plot: PNG figures for the evaluation (latent PCA scatter plots and
# stick-figure filmstrips), written with stb_image_write from libstb-dev.
find_path(NMD_STB_INCLUDE_DIR stb/stb_image_write.h REQUIRED)
add_library(nmd_plot STATIC
  src/draw.cpp
  src/filmstrip.cpp
  src/image.cpp
  src/line_chart.cpp
  src/pca.cpp
  src/png.cpp
  src/scatter.cpp
  src/text.cpp
)
add_library(nmd::plot ALIAS nmd_plot)
target_include_directories(nmd_plot PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
# stb is included as a system header so its own warnings stay out of -Werror.
target_include_directories(nmd_plot SYSTEM PRIVATE ${NMD_STB_INCLUDE_DIR})
target_link_libraries(nmd_plot PUBLIC nmd::core PRIVATE nmd::options)
