# interop/video.h: round trips, seeks, errors and the bare runs (GoogleTest), with PyAV
# (tests/interop/video_judge.py under /usr/bin/python3, Debian python3-av) judging both ways.
d3p_test(interop_video SOURCES ${CMAKE_CURRENT_LIST_DIR}/video_test.cc DEPS d3p::interop)
