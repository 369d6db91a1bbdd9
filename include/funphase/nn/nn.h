// Everything of the nn module in one include.
#pragma once

#include "funphase/nn/attention.h"
#include "funphase/nn/config.h"
#include "funphase/nn/funphase_model.h"
#include "funphase/nn/graph_encoding.h"
#include "funphase/nn/perceiver.h"
#include "funphase/nn/phase_layer.h"
#include "funphase/nn/time_encoding.h"
