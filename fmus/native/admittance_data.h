/*
 * The admittance's discrete state (admittance.c): the switch of
 * model.switch_force.  Co-simulation keeps the dwell switch of rule 2 as the
 * time its force has been on the other side (model.DwellSwitch); Model
 * Exchange as the time that began, and holds each axis' switch between events.
 */
#ifndef QUADCOSIM_ADMITTANCE_DATA_H
#define QUADCOSIM_ADMITTANCE_DATA_H

typedef struct {
    int switch_on;      /* rule 2: whether the switch passes the force */
    double elapsed;     /* co-simulation, rule 2: how long |F^| has been on the other side of the threshold [s] */
    double dwell_since; /* Model Exchange, rule 2: since when it has (NaN: it is not) [s] */
    int passing[3];     /* Model Exchange: whether the switch passes each axis, held between events */
} ModelData;

#endif
