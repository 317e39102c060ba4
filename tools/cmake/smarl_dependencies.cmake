# The libraries smarl's public targets link against, found the way Debian installs them (any
# LibTorch through CMAKE_PREFIX_PATH). Included by the top-level CMakeLists.txt and, installed
# next to it, by smarlConfig.cmake, so that a project using find_package(smarl) resolves the same
# dependencies on its own machine. Defines smarl::torch and smarl::bullet, wrappers of LibTorch's
# and Bullet's variables (Bullet's CMake config gives no targets).
find_package(Torch REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Bullet REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)

if(NOT TARGET smarl::torch)
  # LibTorch headers are SYSTEM so that warnings stay about the including project's code.
  add_library(smarl::torch INTERFACE IMPORTED)
  set_target_properties(smarl::torch PROPERTIES
    INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${TORCH_INCLUDE_DIRS}"
    INTERFACE_INCLUDE_DIRECTORIES "${TORCH_INCLUDE_DIRS}"
    INTERFACE_LINK_LIBRARIES "${TORCH_LIBRARIES}")
endif()
if(NOT TARGET smarl::bullet)
  add_library(smarl::bullet INTERFACE IMPORTED)
  set_target_properties(smarl::bullet PROPERTIES
    INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${BULLET_INCLUDE_DIRS}"
    INTERFACE_INCLUDE_DIRECTORIES "${BULLET_INCLUDE_DIRS}"
    INTERFACE_LINK_LIBRARIES "${BULLET_LIBRARIES}")
endif()
