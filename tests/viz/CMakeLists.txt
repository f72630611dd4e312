# Cairo is linked directly too: the test decodes the PNGs it renders.
hdmnet_add_test(test_viz SOURCES test_plot.cpp test_registration_figures.cpp LIBS hdmnet_viz PkgConfig::CAIRO)
