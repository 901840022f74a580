<?xml version="1.0" encoding="UTF-8"?>
<!-- The LEMS component types of undulate's networks (written by `undulate export neuroml`; the same
     text for every model). Time is in units of 1 ms and membrane potentials in units of 1 mV: the
     dimensionless model's v is v/1mV and its t is t/1ms. The cells extend NeuroML's
     baseCellMembPotCap with a capacitance C of 1 pF, so that a dimensionless current x is the
     current x * 1 pA and C dv/dt = iMemb is the model's dv/dt = f(v) - w + I + I_syn. The
     dimensionless potential is named vn, not V, since XPPAUT (jnml -xpp) does not tell case
     apart. -->
<Lems>

    <ComponentType name="undulateFhnCell" extends="baseCellMembPotCap"
        description="FitzHugh-Nagumo neuron of undulate (model = &quot;fhn&quot;): dv/dt = v - v^3/3 - w + I + I_syn, dw/dt = epsilon (v - gamma w + alpha), in units of 1 mV and 1 ms. C must be 1 pF.">
        <Parameter name="epsilon" dimension="none"/>
        <Parameter name="gamma" dimension="none"/>
        <Parameter name="alpha" dimension="none"/>
        <Parameter name="I" dimension="none" description="constant drive (the model's I_ext)"/>
        <Parameter name="v0" dimension="voltage" description="initial membrane potential"/>
        <Parameter name="w0" dimension="none" description="initial slow variable"/>
        <Constant name="MVOLT" dimension="voltage" value="1mV"/>
        <Constant name="MSEC" dimension="time" value="1ms"/>
        <Constant name="PAMP" dimension="current" value="1pA"/>
        <Attachments name="synapses" type="basePointCurrent"/>
        <Exposure name="w" dimension="none"/>
        <Dynamics>
            <StateVariable name="v" dimension="voltage" exposure="v"/>
            <StateVariable name="w" dimension="none" exposure="w"/>
            <DerivedVariable name="iSyn" dimension="current" exposure="iSyn" select="synapses[*]/i" reduce="add"/>
            <DerivedVariable name="vn" dimension="none" value="v / MVOLT"/>
            <DerivedVariable name="iMemb" dimension="current" exposure="iMemb" value="PAMP * (vn - vn^3 / 3 - w + I) + iSyn"/>
            <TimeDerivative variable="v" value="iMemb / C"/>
            <TimeDerivative variable="w" value="epsilon * (vn - gamma * w + alpha) / MSEC"/>
            <OnStart>
                <StateAssignment variable="v" value="v0"/>
                <StateAssignment variable="w" value="w0"/>
            </OnStart>
        </Dynamics>
    </ComponentType>

    <ComponentType name="undulateKeenerCell" extends="baseCellMembPotCap"
        description="Keener's piecewise-linear neuron of undulate (model = &quot;keener&quot;): as undulateFhnCell with f(v) = (2/3)(2 clamp(v, -1, 1) - v), clamp(v, -1, 1) written (|v + 1| - |v - 1|)/2. C must be 1 pF.">
        <Parameter name="epsilon" dimension="none"/>
        <Parameter name="gamma" dimension="none"/>
        <Parameter name="alpha" dimension="none"/>
        <Parameter name="I" dimension="none" description="constant drive (the model's I_ext)"/>
        <Parameter name="v0" dimension="voltage" description="initial membrane potential"/>
        <Parameter name="w0" dimension="none" description="initial slow variable"/>
        <Constant name="MVOLT" dimension="voltage" value="1mV"/>
        <Constant name="MSEC" dimension="time" value="1ms"/>
        <Constant name="PAMP" dimension="current" value="1pA"/>
        <Attachments name="synapses" type="basePointCurrent"/>
        <Exposure name="w" dimension="none"/>
        <Dynamics>
            <StateVariable name="v" dimension="voltage" exposure="v"/>
            <StateVariable name="w" dimension="none" exposure="w"/>
            <DerivedVariable name="iSyn" dimension="current" exposure="iSyn" select="synapses[*]/i" reduce="add"/>
            <DerivedVariable name="vn" dimension="none" value="v / MVOLT"/>
            <DerivedVariable name="iMemb" dimension="current" exposure="iMemb" value="PAMP * ((2 / 3) * (abs(vn + 1) - abs(vn - 1) - vn) - w + I) + iSyn"/>
            <TimeDerivative variable="v" value="iMemb / C"/>
            <TimeDerivative variable="w" value="epsilon * (vn - gamma * w + alpha) / MSEC"/>
            <OnStart>
                <StateAssignment variable="v" value="v0"/>
                <StateAssignment variable="w" value="w0"/>
            </OnStart>
        </Dynamics>
    </ComponentType>

    <ComponentType name="undulateRectifiedCoupling" extends="baseGradedSynapse"
        description="undulate's rectified one-way diffusive coupling: current into this (post-synaptic) cell D * max(v_peer - v, 0) (dimensionless, times 1 pA), max(x, 0) written (x + |x|)/2. Its peer is a silentSynapse on the pre-synaptic cell.">
        <Parameter name="D" dimension="none"/>
        <Constant name="MVOLT" dimension="voltage" value="1mV"/>
        <Constant name="PAMP" dimension="current" value="1pA"/>
        <Exposure name="i" dimension="current"/>
        <Requirement name="v" dimension="voltage"/>
        <InstanceRequirement name="peer" type="baseGradedSynapse"/>
        <Dynamics>
            <DerivedVariable name="vpeer" dimension="voltage" select="peer/v"/>
            <DerivedVariable name="dv" dimension="none" value="(vpeer - v) / MVOLT"/>
            <DerivedVariable name="i" dimension="current" exposure="i" value="PAMP * D * (dv + abs(dv)) / 2"/>
        </Dynamics>
    </ComponentType>

    <ComponentType name="undulateDiffusiveCoupling" extends="baseGradedSynapse"
        description="undulate's plain one-way diffusive coupling: current into this (post-synaptic) cell D * (v_peer - v) (dimensionless, times 1 pA). Its peer is a silentSynapse on the pre-synaptic cell.">
        <Parameter name="D" dimension="none"/>
        <Constant name="MVOLT" dimension="voltage" value="1mV"/>
        <Constant name="PAMP" dimension="current" value="1pA"/>
        <Exposure name="i" dimension="current"/>
        <Requirement name="v" dimension="voltage"/>
        <InstanceRequirement name="peer" type="baseGradedSynapse"/>
        <Dynamics>
            <DerivedVariable name="vpeer" dimension="voltage" select="peer/v"/>
            <DerivedVariable name="i" dimension="current" exposure="i" value="PAMP * D * (vpeer - v) / MVOLT"/>
        </Dynamics>
    </ComponentType>

</Lems>
