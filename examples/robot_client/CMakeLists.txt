# The robot's side of dcgait: libtorch only (the one inside the torch wheel works).
#   cmake -S examples/robot_client -B build/robot_client \
#         -DCMAKE_PREFIX_PATH="$(python -c 'import torch; print(torch.utils.cmake_prefix_path)')"
#   cmake --build build/robot_client
cmake_minimum_required(VERSION 3.18)
project(dcgait_robot_client CXX)

find_package(Torch REQUIRED)

add_executable(robot_client robot_client.cpp)
target_link_libraries(robot_client PRIVATE "${TORCH_LIBRARIES}")
target_compile_features(robot_client PRIVATE cxx_std_17)
set_target_properties(robot_client PROPERTIES BUILD_RPATH "${TORCH_INSTALL_PREFIX}/lib")
