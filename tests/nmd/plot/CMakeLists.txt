# Tests of nmd::plot: images and PNG round trips, PCA (against known axes and a
# numpy fixture), scatter plots and filmstrips (pixels where they belong).
nmd_add_test(test_plot
  SOURCES
    filmstrip_test.cpp
    image_test.cpp
    line_chart_test.cpp
    pca_test.cpp
    scatter_test.cpp
    stb_image_impl.cpp
  LIBS nmd::plot nmd::io  # io reads the real clip of the filmstrip test
)
target_compile_definitions(test_plot PRIVATE NMD_PLOT_FIXTURE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
