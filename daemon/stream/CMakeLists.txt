# The setpoint stream's wire layout and its C++ client (docs/streaming.md): header only, with no
# dependency, installed for user programs, and the one type of each wire concept qarmd itself
# uses on both ends (the loop, the stream thread).
add_library(qarm_stream INTERFACE)
add_library(qarm::stream ALIAS qarm_stream)
target_include_directories(qarm_stream INTERFACE include)
