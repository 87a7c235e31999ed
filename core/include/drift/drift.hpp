// drift's public API in one include (docs/API.md): scenes, the engine, particles given in
// code, outputs and checkpoints. A field of your own also needs drift/user_field.hpp;
// frames and ParaView output are drift::viz (drift/viz/viewer.hpp, pvtu_writer.hpp).
#pragma once

#include "drift/checkpoint.hpp"
#include "drift/engine.hpp"
#include "drift/error.hpp"
#include "drift/fields.hpp"
#include "drift/grid.hpp"
#include "drift/output.hpp"
#include "drift/scene.hpp"
#include "drift/snapshot.hpp"
#include "drift/version.hpp"
