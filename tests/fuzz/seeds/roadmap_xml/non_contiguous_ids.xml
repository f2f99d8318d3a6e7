<?xml version="1.0" ?>
<Nodes>
  <!-- a <node> in a comment is skipped -->
  <node id="7" x="14" y="36" theta="0.5" c11="1e-4" c12="0" c13="0" c21="0" c22="2e-4" c23="0" c31="0" c32="0" c33="3e-4" />
  <node id='3' x = "7" y="5" theta="-1" c11="1e-4" c12="0" c13="0" c21="0" c22="2e-4" c23="0" c31="0" c32="0" c33="3e-4"/>
</Nodes>
<Edges>
  <edge startVertexID="3" endVertexID="7" successProb="0.25" cost="12.5" />
</Edges>
