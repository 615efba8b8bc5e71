# The private extension module cablerobot._core, re-exported by python/cablerobot.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 REQUIRED CONFIG)

file(GLOB CABLEROBOT_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# NO_EXTRAS: no link-time optimisation; the hot code lives in the (non-LTO) static library, and
# LTO of the module only costs build time on small CI machines.
pybind11_add_module(_core NO_EXTRAS ${CABLEROBOT_BINDING_SOURCES})
target_link_libraries(_core PRIVATE cablerobot)
# The version string of pyproject.toml (SKBUILD_PROJECT_VERSION_FULL keeps suffixes such as
# .dev1 that CMake's numeric PROJECT_VERSION cannot hold).
if(DEFINED SKBUILD_PROJECT_VERSION_FULL)
  set(_python_version "${SKBUILD_PROJECT_VERSION_FULL}")
else()
  set(_python_version "${PROJECT_VERSION}")
endif()
target_compile_definitions(_core PRIVATE CABLEROBOT_VERSION="${_python_version}")
install(TARGETS _core DESTINATION cablerobot)
