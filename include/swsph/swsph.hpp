// swsph public API (no CUDA header needed).
#pragma once
#include "swsph/error.hpp"
#include "swsph/io.hpp"
#include "swsph/mesh.hpp"
#include "swsph/params.hpp"
#include "swsph/scene.hpp"
#include "swsph/solver.hpp"
