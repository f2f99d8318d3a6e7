<?xml version="1.0" ?>
<!-- A roadmap in the authors' format for the 20 m box world (tests/data/firm): it carries no scenario, so
     loaded into another world (six_corridor) its nodes land in walls and are refused, naming the node. -->
<Nodes>
    <node id="0" x="2" y="2" theta="0" c11="1e-4" c12="0" c13="0" c21="0" c22="1e-4" c23="0" c31="0" c32="0" c33="1e-4" />
    <node id="1" x="17" y="17" theta="0" c11="1e-4" c12="0" c13="0" c21="0" c22="1e-4" c23="0" c31="0" c32="0" c33="1e-4" />
    <node id="2" x="5" y="15" theta="1.57" c11="1e-4" c12="0" c13="0" c21="0" c22="1e-4" c23="0" c31="0" c32="0" c33="1e-4" />
    <node id="3" x="15" y="5" theta="-1.57" c11="1e-4" c12="0" c13="0" c21="0" c22="1e-4" c23="0" c31="0" c32="0" c33="1e-4" />
</Nodes>
<Edges>
    <edge startVertexID="0" endVertexID="2" successProb="1" cost="0.05" />
    <edge startVertexID="2" endVertexID="1" successProb="0.9" cost="0.06" />
    <edge startVertexID="0" endVertexID="3" successProb="1" cost="0.05" />
    <edge startVertexID="3" endVertexID="1" successProb="1" cost="0.06" />
</Edges>
