// ego4o_imu in one include: sites, synthesis, tracks, resampling, the noise model, raw <-> free.
#pragma once

#include "pipeline/imu/noise.h"
#include "pipeline/imu/resample.h"
#include "pipeline/imu/sites.h"
#include "pipeline/imu/specific_force.h"
#include "pipeline/imu/synthesize.h"
#include "pipeline/imu/tracks.h"
