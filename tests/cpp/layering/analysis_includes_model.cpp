// Layering check (tests/cpp/layering.cmake): compiled as part of layer "analysis", includes
// a header of layer "model"; must compile: the analyses evaluate the model (its kinematics,
// dynamics and cable geometry).
#include "cablerobot/model/cable_geometry.hpp"
